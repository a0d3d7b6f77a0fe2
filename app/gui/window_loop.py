"""The one window loop of `symnav view` and `symnav edit`: events, update, draw, show, tick.

An app supplies `handle(event)` (every pygame event, quit and resize included: what they
mean is the app's to decide), `update()` (advance its own state by one frame) and `draw()`
(the picture, a surface of the window's size); it stops the loop by setting `running`
to False.
"""

from __future__ import annotations

from typing import Protocol

from symnav.app.media.display import quiet_pygame

quiet_pygame()
import pygame  # noqa: E402  (after quiet_pygame: pygame prints its banner at import)


class WindowApp(Protocol):
    """What `run` drives."""

    running: bool

    def handle(self, event: pygame.event.Event) -> None: ...

    def update(self) -> None: ...

    def draw(self) -> pygame.Surface: ...


def show(picture: pygame.Surface) -> pygame.Surface:
    """Copy `picture` to the window and flip it; returns the window surface."""
    screen = pygame.display.get_surface()
    if screen is None:
        raise pygame.error("no window is open")
    screen.blit(picture, (0, 0))
    pygame.display.flip()
    return screen


def run(app: WindowApp, fps: float, *, max_frames: int | None = None) -> int:
    """Handle events, draw, show and update at most `fps` times a second until `app.running`
    turns False (or `max_frames` frames were shown); returns the number of frames shown."""
    clock = pygame.time.Clock()
    frames = 0
    while app.running and (max_frames is None or frames < max_frames):
        for event in pygame.event.get():
            app.handle(event)
        show(app.draw())
        app.update()
        frames += 1
        clock.tick(fps)
    return frames
