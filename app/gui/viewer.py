"""`symnav view BEST_YAML --track NAME_OR_PATH`: watch a chromosome drive, in a window.

The episode is simulated once when the viewer opens or restarts (a few milliseconds per
hundred ticks) and played back through `app.media.render.Renderer` at the chosen speed; the
pictures are the ones `symnav record` films. Keys: space pauses, r restarts, n restarts with
a new sensor-noise seed, + and − change speed, b toggles beams, q, Esc or closing the window
quits. Tests drive `ViewerApp.handle(event)` and `ViewerApp.frame()` under SDL's dummy
video driver, which they must allow explicitly (`headless=True`).
"""

from __future__ import annotations

import os

import numpy as np

from symnav.agents.episode import Simulation
from symnav.app.gui import window_loop
from symnav.app.media import display
from symnav.app.media.display import DEFAULT_WINDOW, NoDisplayError
from symnav.app.media.record import Framer
from symnav.app.media.render import Renderer
from symnav.app.replay.controller import Controller, load_controller, replay, result_label

import pygame  # isort: skip  (app/media/render.py has silenced pygame's banner)

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0)  # playback speed factors
TICKS_PER_SECOND = 30.0  # [ticks/s] at speed 1x, as `symnav record` films at 30 fps
KEYS = "space pause, r restart, n new noise seed, +/- speed, b beams, q quit"
_FASTER = {pygame.K_PLUS, pygame.K_EQUALS, pygame.K_KP_PLUS}
_SLOWER = {pygame.K_MINUS, pygame.K_KP_MINUS, pygame.K_UNDERSCORE}


class ViewerApp:
    """The viewer window: pygame events → playback state, frames drawn by `Renderer`."""

    def __init__(
        self,
        controller: Controller,
        *,
        size: tuple[int, int] = DEFAULT_WINDOW,
        seed: int | None = None,
        fps: int = 60,
        headless: bool = False,
    ):
        if display.ensure_video_driver() == "dummy" and not headless:
            raise NoDisplayError(
                f"view needs a display ({display.headless_reason()}); "
                "use symnav record to film the episode instead"
            )
        self.controller = controller
        self.fps = fps  # [frames/s] the window's frame rate
        self.seed = seed  # None: the controller's own noise (its training episode's)
        setup = controller.setup
        self.simulation = Simulation(setup, 1)
        self.framer = Framer(setup, self.simulation.total, controller.generation)
        self.screen = display.open_window(size, f"symnav view {controller.path}")
        self.renderer = Renderer(setup.track, size=self.screen.get_size(), even=False, margin=10)
        self.running = True
        self.paused = False
        self.speed_index = SPEEDS.index(1.0)
        self._drive()

    # -- playback ---------------------------------------------------------------------------

    @property
    def speed(self) -> float:
        """Playback speed factor (1 = TICKS_PER_SECOND ticks a second)."""
        return SPEEDS[self.speed_index]

    @property
    def tick(self) -> int:
        """The tick on screen (0 = the start pose)."""
        return min(int(self._position), self.episode.ticks)

    @property
    def finished(self) -> bool:
        """True when the last pose of the episode is on screen."""
        return self.tick >= self.episode.ticks

    def _drive(self) -> None:
        genes = self.controller.genes
        noise = self.controller.noise if self.seed is None else np.random.SeedSequence(self.seed)
        self.episode = replay(self.simulation, genes, noise)
        self._position = 0.0

    def restart(self, *, new_seed: bool = False) -> None:
        """Back to the start pose; with `new_seed`, drive again with the next noise seed."""
        if new_seed:
            self.seed = 0 if self.seed is None else self.seed + 1
            self._drive()
        self._position = 0.0
        self.paused = False

    def advance(self) -> None:
        """Move playback on by one window frame (nothing while paused or at the end)."""
        if not self.paused and not self.finished:
            self._position += self.speed * TICKS_PER_SECOND / self.fps

    def update(self) -> None:
        """The window loop's per-frame step: advance playback."""
        self.advance()

    # -- events -----------------------------------------------------------------------------

    def handle(self, event: pygame.event.Event) -> None:
        """Apply one pygame event."""
        if event.type == pygame.QUIT:
            self.running = False
        elif event.type == pygame.VIDEORESIZE:
            self.renderer.resize(event.size)
        elif event.type == pygame.KEYDOWN:
            self._key(event.key, getattr(event, "unicode", ""))

    def _key(self, key: int, text: str) -> None:
        if key in (pygame.K_q, pygame.K_ESCAPE):
            self.running = False
        elif key == pygame.K_SPACE:
            self.paused = not self.paused
        elif key == pygame.K_r:
            self.restart()
        elif key == pygame.K_n:
            self.restart(new_seed=True)
        elif key == pygame.K_b:
            self.renderer.show_beams = not self.renderer.show_beams
        elif key in _FASTER or text == "+":
            self.speed_index = min(self.speed_index + 1, len(SPEEDS) - 1)
        elif key in _SLOWER or text in ("-", "−"):
            self.speed_index = max(self.speed_index - 1, 0)

    # -- drawing ----------------------------------------------------------------------------

    def status(self) -> str:
        """The playback line: speed, pause, noise seed."""
        state = "paused" if self.paused else ("end: r restarts" if self.finished else "playing")
        noise = "training episode's" if self.seed is None else self.seed
        return f"{state}  |  speed {self.speed:g}x  |  noise seed {noise}"

    def draw(self) -> pygame.Surface:
        """The picture of the current tick, with the playback lines (off-screen)."""
        run, k = self.episode, self.tick
        done = k >= run.ticks
        snapshot = self.framer.snapshot(
            k,
            run.poses[k],
            run.ranges[k],
            float(run.best[k]),
            run.poses[: k + 1, :2],
            result=result_label(run.outcome, run.max_ticks) if done else None,
            crashed=done and bool(run.outcome.collided[0]),
        )
        surf = self.renderer.draw(snapshot)
        where = (6, self.renderer.size[1] - 6)
        self.renderer.text_panel([self.status(), KEYS], where, anchor="bottomleft")
        return surf

    def frame(self) -> pygame.Surface:
        """Draw the current tick to the window and return the window surface."""
        return window_loop.show(self.draw())

    def run(self, *, max_frames: int | None = None) -> None:
        """Handle events, draw and advance until the user quits (or after `max_frames`)."""
        window_loop.run(self, self.fps, max_frames=max_frames)

    def close(self) -> None:
        """Close the window."""
        display.close_window()


def run_viewer(
    best_yaml: str | os.PathLike,
    *,
    track: str | os.PathLike | None = None,
    size: tuple[int, int] = DEFAULT_WINDOW,
    seed: int | None = None,
    overrides: list[str] | tuple[str, ...] = (),
) -> int:
    """`symnav view`: open the viewer on best.yaml (or a run folder); returns an exit code.

    Raises `ControllerError`/`TrackFormatError` for bad files and `NoDisplayError` when
    there is no display.
    """
    controller = load_controller(best_yaml, track, seed, overrides)
    app = ViewerApp(controller, size=size)
    try:
        app.run()
    finally:
        app.close()
    return 0
