"""The shared window loop: events to the app, then draw, show, update and tick, frame by frame."""

from __future__ import annotations

import pygame
import pytest

from symnav.app.gui import window_loop
from symnav.app.media import display


class Recorder:
    """A window app that logs what the loop asks of it and quits on pygame.QUIT."""

    def __init__(self, size: tuple[int, int]):
        self.running = True
        self.log: list[str] = []
        self.picture = pygame.Surface(size)
        self.picture.fill((10, 200, 30))

    def handle(self, event: pygame.event.Event) -> None:
        self.log.append(pygame.event.event_name(event.type))
        if event.type == pygame.QUIT:
            self.running = False

    def update(self) -> None:
        self.log.append("update")

    def draw(self) -> pygame.Surface:
        self.log.append("draw")
        return self.picture


@pytest.fixture
def app():
    screen = display.open_window((40, 30), "window loop")
    pygame.event.clear()
    yield Recorder(screen.get_size())
    display.close_window()


def test_each_frame_draws_shows_then_updates(app):
    assert window_loop.run(app, 1000, max_frames=3) == 3
    assert app.log == ["draw", "update"] * 3
    assert tuple(pygame.display.get_surface().get_at((5, 5)))[:3] == (10, 200, 30)


def test_events_reach_the_app_and_quitting_ends_after_that_frame(app):
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_a, mod=0, unicode="a"))
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    assert window_loop.run(app, 1000, max_frames=50) == 1
    assert app.log == ["KeyDown", "Quit", "draw", "update"]
    assert window_loop.run(app, 1000) == 0  # not running: nothing drawn


def test_show_needs_an_open_window(app):
    display.close_window()
    with pytest.raises(pygame.error, match="no window"):
        window_loop.show(app.picture)
