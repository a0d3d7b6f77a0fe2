"""symnav view driven with scripted pygame events under the dummy video driver; edit refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pygame
import pytest

from symnav.app.cli.main import main
from symnav.app.gui.viewer import SPEEDS, TICKS_PER_SECOND, NoDisplayError, ViewerApp
from symnav.app.replay.controller import load_controller


@pytest.fixture(scope="module")
def controller(tmp_path_factory, train_tiny_run):
    return load_controller(train_tiny_run(tmp_path_factory.mktemp("run") / "run"))


@pytest.fixture
def viewer(controller):
    app = ViewerApp(controller, size=(500, 200), fps=30, headless=True)
    yield app
    app.close()


def _key(app: ViewerApp, key: int, text: str = "") -> None:
    app.handle(pygame.event.Event(pygame.KEYDOWN, key=key, mod=0, unicode=text))


def _frames(app: ViewerApp, n: int) -> None:
    for _ in range(n):
        app.frame()
        app.advance()


def _pixels(app: ViewerApp) -> np.ndarray:
    return pygame.surfarray.array3d(app.frame()).copy()


def test_refuses_to_open_without_a_display(controller):
    with pytest.raises(NoDisplayError, match="needs a display"):
        ViewerApp(controller)


@pytest.mark.parametrize(
    ("platform", "display", "reason"),
    [
        ("linux", None, "no DISPLAY or WAYLAND_DISPLAY set"),
        ("linux", ":0", "SDL_VIDEODRIVER=dummy is set"),
        ("darwin", None, "SDL_VIDEODRIVER=dummy is set"),
    ],
)
def test_the_refusal_says_why(controller, monkeypatch, platform, display, reason):
    monkeypatch.setattr("sys.platform", platform)
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setenv("DISPLAY", display or "")
    if display is None:
        monkeypatch.delenv("DISPLAY")
    with pytest.raises(NoDisplayError, match=rf"^view needs a display \({reason}\); use symnav"):
        ViewerApp(controller)


def test_cli_view_refuses_headless(tmp_path, capsys, train_tiny_run):
    folder = train_tiny_run(tmp_path / "run", generations=1)
    assert main(["view", str(folder / "best.yaml")]) == 2
    assert "needs a display" in capsys.readouterr().err


def test_plays_at_one_tick_a_frame_at_speed_one(viewer):
    assert viewer.tick == 0 and viewer.speed == 1.0
    _frames(viewer, 10)
    assert viewer.tick == round(10 * TICKS_PER_SECOND / viewer.fps)


def test_space_pauses_and_resumes(viewer):
    _frames(viewer, 3)
    _key(viewer, pygame.K_SPACE)
    assert viewer.paused and "paused" in viewer.status()
    before = viewer.tick
    _frames(viewer, 5)
    assert viewer.tick == before
    _key(viewer, pygame.K_SPACE)
    _frames(viewer, 2)
    assert viewer.tick == before + 2


def test_plus_and_minus_change_speed(viewer):
    _key(viewer, pygame.K_PLUS)
    _key(viewer, pygame.K_EQUALS, "+")
    assert viewer.speed == 4.0
    start = viewer.tick
    _frames(viewer, 3)
    assert viewer.tick == start + 12
    for _ in range(len(SPEEDS) + 2):
        _key(viewer, pygame.K_MINUS, "-")
    assert viewer.speed == SPEEDS[0]
    for _ in range(len(SPEEDS) + 2):
        _key(viewer, pygame.K_KP_PLUS)
    assert viewer.speed == SPEEDS[-1]


def test_r_restarts_and_the_episode_ends_on_its_result(viewer):
    _key(viewer, pygame.K_PLUS)
    _key(viewer, pygame.K_PLUS)
    _key(viewer, pygame.K_PLUS)
    _frames(viewer, 200)
    assert viewer.finished and viewer.tick == viewer.episode.ticks
    assert "end" in viewer.status()
    _frames(viewer, 2)
    assert viewer.tick == viewer.episode.ticks  # stays on the last pose
    _key(viewer, pygame.K_r)
    assert viewer.tick == 0 and not viewer.finished and not viewer.paused


def test_b_toggles_beams(viewer):
    with_beams = _pixels(viewer)
    _key(viewer, pygame.K_b)
    assert not viewer.renderer.show_beams
    without = _pixels(viewer)
    assert (with_beams != without).any(axis=-1).sum() > 50
    _key(viewer, pygame.K_b)
    assert viewer.renderer.show_beams
    assert np.array_equal(_pixels(viewer), with_beams)


def test_n_drives_again_with_the_next_noise_seed(viewer):
    assert viewer.seed is None  # the training episode's own noise
    _frames(viewer, 4)
    _key(viewer, pygame.K_n)
    assert viewer.seed == 0 and viewer.tick == 0
    _key(viewer, pygame.K_n)
    assert viewer.seed == 1


def test_the_frame_follows_the_car(viewer):
    first = _pixels(viewer)
    _frames(viewer, 20)
    assert (first != _pixels(viewer)).any()


def test_resize_refits_the_picture(viewer):
    viewer.handle(pygame.event.Event(pygame.VIDEORESIZE, size=(300, 120), w=300, h=120))
    assert viewer.renderer.size == (300, 120)
    viewer.frame()


@pytest.mark.parametrize(
    "event",
    [
        pygame.event.Event(pygame.KEYDOWN, key=pygame.K_q, mod=0, unicode="q"),
        pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE, mod=0, unicode=""),
        pygame.event.Event(pygame.QUIT),
    ],
)
def test_q_escape_or_closing_quits(viewer, event):
    viewer.handle(event)
    assert not viewer.running


def test_run_loop_stops_on_a_posted_quit(viewer):
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_q, mod=0, unicode="q"))
    viewer.run(max_frames=500)
    assert not viewer.running and viewer.tick <= 2


def test_window_title_names_the_file(viewer):
    assert Path(pygame.display.get_caption()[0].split()[-1]).name == "best.yaml"


# ---------------------------------------------------------------- symnav edit: what it refuses


def test_edit_refuses_a_builtin_name_with_a_copy_hint(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["edit", "map1"]) == 2
    err = capsys.readouterr().err
    assert "built-in track" in err and "cp " in err and "map1.yaml" in err
    assert not (tmp_path / "map1").exists()


def test_edit_refuses_new_files_without_yaml_or_folder(tmp_path, capsys):
    assert main(["edit", str(tmp_path / "notes")]) == 2
    assert "needs a .yaml name" in capsys.readouterr().err
    assert main(["edit", str(tmp_path / "missing" / "t.yaml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_edit_needs_a_display(tmp_path, capsys):
    assert main(["edit", str(tmp_path / "new.yaml")]) == 2
    assert "needs a display" in capsys.readouterr().err
    assert not (tmp_path / "new.yaml").exists()
