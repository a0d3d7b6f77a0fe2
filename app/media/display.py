"""SDL set-up for drawing: the window's default size, the video driver, no audio.

SDL's dummy (headless) video driver is chosen only where no display can be opened: on
Linux and the BSDs without DISPLAY or WAYLAND_DISPLAY. macOS and Windows keep SDL's own
driver, and an explicit SDL_VIDEODRIVER always wins. pygame is imported inside the
functions here, so importing this module (or a CLI that imports it) stays free of pygame.
"""

from __future__ import annotations

import os
import sys
import warnings
from typing import Any

DEFAULT_WINDOW = (1100, 760)  # [px] (width, height) of the viewer's and the editor's window
_OWN_DISPLAY = ("darwin", "win32")  # platforms whose SDL driver needs no DISPLAY variable


class NoDisplayError(RuntimeError):
    """There is no display to open a window on."""


def quiet_pygame() -> None:
    """Hide pygame's import banner and keep SDL audio silent; call before `import pygame`."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")


def import_pygame() -> Any:
    """pygame, imported quietly: its banner hidden, and the warnings its import of
    pkg_resources raises (pkg_resources' deprecation, and its note that the namespace package
    symnav was imported before it) kept out of callers that turn warnings into errors (a
    Gymnasium environment checker)."""
    quiet_pygame()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="pkg_resources is deprecated")
        warnings.filterwarnings("ignore", message="Module .* was already imported from")
        warnings.filterwarnings("ignore", message="Deprecated call to `pkg_resources")
        import pygame
    return pygame


def lacks_display() -> bool:
    """True on Linux/BSD (not macOS or Windows) when neither DISPLAY nor WAYLAND_DISPLAY is set."""
    if sys.platform in _OWN_DISPLAY:
        return False
    return not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def ensure_video_driver() -> str | None:
    """Pick SDL's dummy video driver when no display can be opened; return the driver set.

    An explicit SDL_VIDEODRIVER is left alone; None means SDL chooses its own driver.
    Audio is always the dummy driver unless SDL_AUDIODRIVER is set.
    """
    quiet_pygame()
    if "SDL_VIDEODRIVER" not in os.environ and lacks_display():
        os.environ["SDL_VIDEODRIVER"] = "dummy"
    return os.environ.get("SDL_VIDEODRIVER")


def headless_reason() -> str:
    """Why no window appears, for messages such as "view needs a display (...)"."""
    if lacks_display():
        return "no DISPLAY or WAYLAND_DISPLAY set"
    return f"SDL_VIDEODRIVER={os.environ.get('SDL_VIDEODRIVER', '')} is set"


def open_window(size: tuple[int, int], title: str, *, resizable: bool = True) -> Any:
    """Initialise only pygame's display and font modules and open a window of `size` px.

    Returns the window surface. Safe headless: the dummy driver gives an off-screen surface.
    Raises `NoDisplayError` when SDL finds no video device to open the window on.
    """
    ensure_video_driver()
    import pygame

    try:
        pygame.display.init()
        driver = pygame.display.get_driver()
        if driver == "offscreen" and os.environ.get("SDL_VIDEODRIVER") != "offscreen":
            # SDL found no display it could open (a stale DISPLAY) and fell back to drawing
            # off screen: no window would appear, and the window loop would wait for ever.
            pygame.display.quit()
            shown = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
            raise NoDisplayError(f"cannot open a window: no display answers at {shown!r}")
        flags = pygame.RESIZABLE if resizable else 0
        screen = pygame.display.set_mode((max(1, size[0]), max(1, size[1])), flags)
    except pygame.error as exc:
        raise NoDisplayError(f"cannot open a window: {exc}") from None
    pygame.font.init()
    pygame.display.set_caption(title)
    pygame.key.set_repeat(300, 40)
    return screen


def close_window() -> None:
    """Close the window (fonts stay initialised: renderers may still hold Font objects)."""
    import pygame

    pygame.display.quit()
