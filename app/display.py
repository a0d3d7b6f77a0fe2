"""SDL set-up for drawing: a headless video driver when there is no display, no audio.

pygame is imported inside the functions here, so importing this module (or a CLI that
imports it) stays free of pygame.
"""

from __future__ import annotations

import os
from typing import Any


def quiet_pygame() -> None:
    """Hide pygame's import banner and keep SDL audio silent; call before `import pygame`."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")


def ensure_video_driver() -> str | None:
    """Pick SDL's dummy video driver when there is no display; return the driver chosen.

    An explicit SDL_VIDEODRIVER is left alone; so is a session with DISPLAY or
    WAYLAND_DISPLAY set. Audio is always the dummy driver unless SDL_AUDIODRIVER is set.
    """
    quiet_pygame()
    has_display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if "SDL_VIDEODRIVER" not in os.environ and not has_display and os.name != "nt":
        os.environ["SDL_VIDEODRIVER"] = "dummy"
    return os.environ.get("SDL_VIDEODRIVER")


def is_headless() -> bool:
    """True when SDL will draw to the dummy driver (no window appears)."""
    return os.environ.get("SDL_VIDEODRIVER") == "dummy"


def open_window(size: tuple[int, int], title: str, *, resizable: bool = True) -> Any:
    """Initialise only pygame's display and font modules and open a window of `size` px.

    Returns the window surface. Safe headless: the dummy driver gives an off-screen surface.
    """
    ensure_video_driver()
    import pygame

    pygame.display.init()
    pygame.font.init()
    flags = pygame.RESIZABLE if resizable else 0
    screen = pygame.display.set_mode((max(1, size[0]), max(1, size[1])), flags)
    pygame.display.set_caption(title)
    pygame.key.set_repeat(300, 40)
    return screen


def close_window() -> None:
    """Close the window (fonts stay initialised: renderers may still hold Font objects)."""
    import pygame

    pygame.display.quit()
