"""SDL's video driver per platform, the no-display messages, and the one default window size."""

from __future__ import annotations

import inspect
import os
import sys

import pygame
import pytest

from symnav.app.gui.editor import EditorApp, run_editor
from symnav.app.gui.viewer import ViewerApp, run_viewer
from symnav.app.media import display
from symnav.app.media.display import DEFAULT_WINDOW, NoDisplayError


@pytest.fixture
def session(monkeypatch):
    """`session(platform, **environment)`: sys.platform and the display variables, else unset."""

    def set_up(platform: str, **variables: str) -> None:
        monkeypatch.setattr(sys, "platform", platform)
        for name in ("SDL_VIDEODRIVER", "DISPLAY", "WAYLAND_DISPLAY"):
            monkeypatch.setenv(name, "")  # recorded, so the test's changes are undone
            monkeypatch.delenv(name)
        for name, value in variables.items():
            monkeypatch.setenv(name, value)

    return set_up


@pytest.mark.parametrize(
    ("platform", "variables", "driver"),
    [
        ("linux", {}, "dummy"),
        ("freebsd14", {}, "dummy"),
        ("linux", {"DISPLAY": ":0"}, None),
        ("linux", {"WAYLAND_DISPLAY": "wayland-0"}, None),
        ("darwin", {}, None),  # macOS: SDL's Cocoa driver needs no DISPLAY
        ("win32", {}, None),
        ("linux", {"SDL_VIDEODRIVER": "x11"}, "x11"),  # an explicit driver always wins
        ("darwin", {"SDL_VIDEODRIVER": "dummy"}, "dummy"),
    ],
)
def test_the_dummy_driver_only_where_no_display_can_open(session, platform, variables, driver):
    session(platform, **variables)
    assert display.ensure_video_driver() == driver
    assert os.environ.get("SDL_VIDEODRIVER") == driver


@pytest.mark.parametrize(
    ("platform", "variables", "reason"),
    [
        ("linux", {}, "no DISPLAY or WAYLAND_DISPLAY set"),
        ("linux", {"SDL_VIDEODRIVER": "dummy"}, "no DISPLAY or WAYLAND_DISPLAY set"),
        ("linux", {"DISPLAY": ":0", "SDL_VIDEODRIVER": "dummy"}, "SDL_VIDEODRIVER=dummy is set"),
        ("darwin", {"SDL_VIDEODRIVER": "dummy"}, "SDL_VIDEODRIVER=dummy is set"),
    ],
)
def test_the_reason_names_what_made_it_headless(session, platform, variables, reason):
    session(platform, **variables)
    display.ensure_video_driver()
    assert display.headless_reason() == reason


def test_a_missing_video_device_is_no_display_error(monkeypatch):
    def no_device() -> None:
        raise pygame.error("No available video device")

    monkeypatch.setattr(pygame.display, "init", no_device)
    with pytest.raises(NoDisplayError, match="cannot open a window: No available video device"):
        display.open_window((20, 10), "no device")


def test_viewer_and_editor_windows_default_to_one_size():
    assert DEFAULT_WINDOW == (1100, 760)
    for function in (ViewerApp.__init__, run_viewer, EditorApp.__init__, run_editor):
        assert inspect.signature(function).parameters["size"].default == DEFAULT_WINDOW
