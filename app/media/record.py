"""`symnav record`: film a chromosome's episode into an H.264 MP4, frame by frame.

Frame k shows the car at its pose after tick k (k = 0 is the start pose), the beams it
measured there (the readings it steers by on tick k + 1), its trail so far and a HUD. An
episode of T ticks gives T + 1 frames, then its last frame is held for `hold` seconds
(round(hold * fps) more frames). Frames go to the encoder while the simulation runs
(`Simulation.run(on_tick=...)`), so memory does not grow with the episode's length. The MP4
(H.264, yuv420p, even sides, `+faststart`) is written by PyAV to a hidden temporary file
beside the output and renamed over it only once complete.

The sensor noise of a replay is, by default, the noise its training episode had (best.yaml's
`noise_seed`); `seed=N` replays with `SeedSequence(N)` instead, as in `symnav evaluate`.
Loading the controller and whole-episode replays (no drawing) live in `app.replay.controller`.
"""

from __future__ import annotations

import errno
import math
import os
import queue
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from symnav.agents.episode import Outcome, Setup, Simulation
from symnav.app.media import display, yuv420
from symnav.app.media.h264 import CRF, PRESET, TUNE
from symnav.app.media.render import Beams, Renderer, Snapshot
from symnav.app.replay.controller import (
    Replay,
    load_controller,
    replay,
    result_label,
)
from symnav.physics.sensors import beam_angles
from symnav.physics.vehicle import front_centres
from symnav.tracks.infra import atomic_file

import pygame  # isort: skip  (app/media/render.py has silenced pygame's banner)

DEFAULT_FPS = 30  # [frames/s]
DEFAULT_HOLD = 1.0  # [s] the last frame of each episode stays this long


class Framer:
    """Snapshots of one car: pose, beams, trail and HUD (tick, steering, progress, fitness)."""

    def __init__(self, setup: Setup, total: float, generation: int | None = None):
        self.setup = setup
        self.total = total  # [px] progress at the goal
        self.generation = generation

    def hud(self, tick: int, pose: np.ndarray, best: float, result: str | None) -> list:
        """HUD rows: tick, steering [deg], progress [%], fitness so far, generation, result."""
        fitness = best * best / tick if tick > 0 else 0.0
        progress = 100.0 * best / self.total if self.total > 0 else 100.0
        rows = [
            ("tick", f"{tick}"),
            ("steering", f"{math.degrees(pose[3]):+.1f} deg"),
            ("progress", f"{progress:.1f} %"),
            ("fitness", f"{fitness:.1f}"),
        ]
        if self.generation is not None:
            rows.append(("generation", f"{self.generation}"))
        if result is not None:
            rows.append(("result", result))
        return rows

    def snapshot(
        self,
        tick: int,
        pose: np.ndarray,
        ranges: np.ndarray | None,
        best: float,
        trail: np.ndarray,
        *,
        result: str | None = None,
        crashed: bool = False,
        extra_hud: tuple[tuple[str, str], ...] = (),
    ) -> Snapshot:
        """The frame of `pose` (x, y, θ, δ) after `tick` ticks.

        `ranges` (beams,) [px] were measured at `pose`; `best` is the best progress so far
        [px]; `trail` (K, 2) [px] the path up to the pose.
        """
        beams = None
        if ranges is not None:
            spec = self.setup.sensor
            beams = Beams(
                origins=front_centres(pose[None, :], self.setup.vehicle),
                angles=beam_angles(pose[None, 2], spec),
                ranges=np.asarray(ranges, dtype=float)[None, :],
                max_range=spec.max_range,
            )
        v = self.setup.vehicle
        return Snapshot(
            track=self.setup.track,
            cars=pose[None, :3],
            car_size=(v.length, v.width),
            beams=beams,
            trail=trail,
            hud=(*self.hud(tick, pose, best, result), *extra_hud),
            crashed=np.array([crashed]),
        )


def film_episode(
    simulation: Simulation,
    genes: np.ndarray,
    seed: np.random.SeedSequence,
    framer: Framer,
    emit: Callable[[Snapshot], None],
) -> Outcome:
    """Drive one episode of `genes` and `emit` a snapshot per pose (`film_replay`)."""
    run = replay(simulation, genes, seed)
    film_replay(run, framer, emit)
    return run.outcome


def film_replay(run: Replay, framer: Framer, emit: Callable[[Snapshot], None]) -> None:
    """`emit` a snapshot per pose of a driven episode: ticks + 1 of them, each pose with the
    readings taken there and the best progress before it; the last one carries the result
    and the crash colour."""
    ticks, outcome = run.ticks, run.outcome
    for tick in range(ticks):
        emit(framer.snapshot(tick, run.poses[tick], run.ranges[tick], run.best[tick],
                             run.poses[: tick + 1, :2]))  # fmt: skip
    emit(
        framer.snapshot(
            ticks,
            run.poses[ticks],
            run.ranges[ticks],
            float(outcome.progress[0]),
            run.poses[: ticks + 1, :2],
            result=result_label(outcome, run.max_ticks),
            crashed=bool(outcome.collided[0]),
        )
    )


# ---------------------------------------------------------------- the encoder


class EncoderError(RuntimeError):
    """This PyAV build has no H.264 encoder."""


def _h264_encoder(av) -> str:
    """libx264 (in PyAV's wheels), else OpenH264."""
    for name in ("libx264", "libopenh264"):
        try:
            av.codec.Codec(name, "w")
        except ValueError:  # UnknownCodecError
            continue
        return name
    raise EncoderError("this PyAV has no H.264 encoder (libx264 or libopenh264)")


QUEUE_FRAMES = 8
"""Converted frames that wait for the encoder's thread."""


class Mp4Writer:
    """H.264 (libx264, yuv420p) MP4 through PyAV; written to a temporary file, then renamed.

    The caller's thread converts each frame to YUV 4:2:0 (app/media/yuv420.py; for a surface drawn
    by a Renderer, only the rectangles its `changed` names); a second thread encodes it while
    the caller draws the next. An error on that thread is raised by the next call. Use as a
    context manager: on an exception the thread stops, the temporary file is removed and `out`
    is left as it was. Frames are RGB or RGBX arrays or pygame surfaces of the size given,
    both sides even.
    """

    def __init__(
        self,
        out: str | os.PathLike,
        size: tuple[int, int],
        fps: int = DEFAULT_FPS,
        *,
        crf: int = CRF,
        preset: str = PRESET,
        tune: str | None = TUNE,
    ):
        import av

        tune = None if tune == "none" else tune
        width, height = size
        if width % 2 or height % 2 or width < 2 or height < 2:
            raise ValueError(f"H.264 in yuv420p needs even frame sides (got {width}x{height})")
        self.out = Path(out)
        self.size = (width, height)
        self.fps = fps
        self.frames = 0
        # Checked like every output (atomic_file.check_target); its mode is the old file's
        # or a new file's, not mkstemp's 0600: a video is for sharing.
        fd, self.partial = atomic_file.open_temporary(self.out, ".partial")
        os.close(fd)
        self._av = av
        self._thread: threading.Thread | None = None
        self._container = av.open(
            str(self.partial), mode="w", format="mp4", options={"movflags": "+faststart"}
        )
        try:
            stream = self._container.add_stream(_h264_encoder(av), rate=fps)
            stream.width, stream.height = width, height
            stream.pix_fmt = "yuv420p"
            stream.codec_context.time_base = Fraction(1, fps)
            if stream.codec_context.name == "libx264":
                options = {"crf": str(crf), "preset": preset}
                stream.options = options | ({"tune": tune} if tune else {})
        except BaseException:
            self.abort()
            raise
        self._stream = stream
        self._yuv = np.zeros((height * 3 // 2, width), np.uint8)  # the last frame, converted
        self._fresh = True  # no frame converted yet
        self._frames: queue.Queue = queue.Queue(QUEUE_FRAMES)
        self._error: BaseException | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._encode_loop, name="mp4-encode", daemon=True)
        self._thread.start()

    def write(self, image: np.ndarray) -> None:
        """Encode one frame: an RGB (H, W, 3) or RGBX (H, W, 4) uint8 array."""
        if image.shape[:2] != (self.size[1], self.size[0]) or image.shape[2:] not in ((3,), (4,)):
            raise ValueError(
                f"frame of shape {image.shape}, expected ({self.size[1]}, {self.size[0]}, 3 or 4)"
            )
        layout = "RGB" if image.shape[2] == 3 else "RGBX"
        yuv420.to_yuv420(np.asarray(image, dtype=np.uint8), layout, self._yuv)
        self._fresh = False
        self._send()

    def write_surface(
        self, surface: pygame.Surface, changed: Sequence[pygame.Rect] | None = None
    ) -> None:
        """Encode a pygame surface of the writer's size. `changed`: where it differs from the
        frame written before it (a Renderer's `changed` after drawing it); None: anywhere."""
        width, height = surface.get_size()
        layout = _surface_layout(surface)
        if (width, height) != self.size or layout is None:
            self.write(_surface_rgb(surface))  # (another size is refused there)
            return
        pixels = np.frombuffer(surface.get_view("1"), dtype=np.uint8).reshape(height, -1)
        pixels = pixels[:, : 4 * width]
        if changed is None or self._fresh:
            yuv420.to_yuv420(pixels, layout, self._yuv)
        else:
            for rect in changed:
                yuv420.convert_rect(pixels, layout, self._yuv, _even_box(rect, self.size))
        self._fresh = False
        self._send()

    def repeat(self, count: int) -> None:
        """The last frame `count` more times (converted once)."""
        if self._fresh:
            raise ValueError("no frame to repeat yet")
        for _ in range(count):
            self._put("again")

    def close(self) -> Path:
        """Flush the encoder, finish the file and move it to `out`; returns `out`."""
        self._put("end")
        if self._thread is not None:
            self._thread.join()
        self._raise_error()
        try:
            self._container.close()
            with open(self.partial, "rb+") as fh:
                os.fsync(fh.fileno())
        except OSError as exc:
            raise self._named(exc) from None
        atomic_file.commit(self.partial, self.out)
        return self.out

    def abort(self) -> None:
        """Stop the encoder's thread and drop the unfinished file."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join()
        try:
            self._container.close()
        except Exception:  # noqa: BLE001  (already failing; the file is discarded anyway)
            pass
        atomic_file.discard(self.partial)

    def __enter__(self) -> Mp4Writer:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is not None:
            self.abort()
            return
        try:
            self.close()
        except BaseException:
            self.abort()
            raise

    def _send(self) -> None:
        """Queue the converted frame (PyAV copies it) for the encoder."""
        self._put(self._av.VideoFrame.from_ndarray(self._yuv, format="yuv420p"))

    def _put(self, item) -> None:
        """Queue a frame, "again" or "end", waiting while the queue is full; raises what the
        encoder's thread raised."""
        while True:
            self._raise_error()
            try:
                self._frames.put(item, timeout=0.05)
                break
            except queue.Full:
                continue
        if not (isinstance(item, str) and item == "end"):
            self.frames += 1

    def _raise_error(self) -> None:
        if self._error is not None:
            raise self._named(self._error)

    def _named(self, exc: BaseException) -> BaseException:
        """An OSError about the unfinished file (a full disk) as one about `out`, the file
        the user named: `cannot write OUT: reason`."""
        if isinstance(exc, OSError) and not isinstance(exc, atomic_file.WriteError):
            reason = exc.strerror or str(exc)
            return atomic_file.WriteError(exc.errno or errno.EIO, reason, str(self.out))
        return exc

    def _encode_loop(self) -> None:
        frame = None
        pts = 0
        try:
            while not self._stop.is_set():
                try:
                    item = self._frames.get(timeout=0.05)
                except queue.Empty:
                    continue
                if isinstance(item, str) and item == "end":
                    self._container.mux(self._stream.encode(None))
                    return
                if not isinstance(item, str):  # ("again": the last frame once more)
                    frame = item
                    frame.time_base = Fraction(1, self.fps)
                frame.pts = pts
                self._container.mux(self._stream.encode(frame))
                pts += 1
        except BaseException as exc:  # noqa: BLE001  (raised again on the caller's thread)
            self._error = exc


def _even_box(rect: pygame.Rect, size: tuple[int, int]) -> tuple[int, int, int, int]:
    """`rect` clipped to the frame and grown to even corners: (x0, y0, x1, y1)."""
    width, height = size
    x0 = max(0, min(width, rect.left)) // 2 * 2
    y0 = max(0, min(height, rect.top)) // 2 * 2
    x1 = min(width, -(-max(0, rect.right) // 2) * 2)
    y1 = min(height, -(-max(0, rect.bottom) // 2) * 2)
    return x0, y0, max(x0, x1), max(y0, y1)


def _surface_layout(surface: pygame.Surface) -> str | None:
    """The LAYOUTS name of a 32-bit surface's memory (B, G, R, X on a common surface), or
    None for another kind of surface."""
    if surface.get_bitsize() != 32:
        return None
    return {(16, 8, 0): "BGRX", (0, 8, 16): "RGBX"}.get(tuple(surface.get_shifts()[:3]))


def _surface_rgb(surface: pygame.Surface) -> np.ndarray:
    width, height = surface.get_size()
    data = pygame.image.tobytes(surface, "RGB")
    return np.frombuffer(data, dtype=np.uint8).reshape(height, width, 3)


# ---------------------------------------------------------------- public


@dataclass(frozen=True)
class EpisodeResult:
    """One filmed episode."""

    generation: int | None
    ticks: int
    frames: int  # ticks + 1 + held frames
    result: str  # goal, crashed, tick cap or stalled
    success: bool
    collided: bool
    fitness: float  # [px^2/tick]
    progress: float  # [1] fraction of the track


@dataclass(frozen=True)
class RecordSummary:
    """What a recording wrote. `ticks` add up over episodes; `success` is the last one's."""

    path: Path
    frames: int
    size: tuple[int, int]  # (width, height) [px]
    fps: int
    seconds: float  # [s] wall time of simulating, drawing and encoding
    episodes: tuple[EpisodeResult, ...]

    @property
    def ticks(self) -> int:
        return sum(e.ticks for e in self.episodes)

    @property
    def success(self) -> bool:
        return bool(self.episodes) and self.episodes[-1].success


def warm_up() -> None:
    """Import and compile what filming needs (PyAV, the YUV kernels), so that a first
    recording does not wait for it: `symnav train` calls it on a thread while its workers
    evaluate."""
    import av  # noqa: F401

    frame = np.zeros((2, 8), np.uint8)  # (one 2 x 2 BGRX picture)
    yuv420.to_yuv420(frame, "BGRX", np.empty((3, 2), np.uint8))
    yuv420.convert_rect(
        np.zeros((4, 16), np.uint8)[:2], "BGRX", np.empty((6, 4), np.uint8), (0, 0, 2, 2)
    )


def record_episodes(
    setup: Setup,
    items: Sequence[tuple[int | None, np.ndarray]],
    out: str | os.PathLike,
    *,
    seed: int = 0,
    **film: Any,
) -> RecordSummary:
    """Film one episode per (generation, genes[, noise SeedSequence]) item into one MP4
    (`record_replays`, whose keywords `film` takes). An item without its own SeedSequence
    drives with `SeedSequence(seed)`."""
    simulation = Simulation(setup, 1)
    runs = [
        (generation, replay(simulation, np.asarray(genes, float),
                            noise[0] if noise else np.random.SeedSequence(seed)))
        for generation, genes, *noise in items
    ]  # fmt: skip
    return record_replays(setup, runs, out, **film)


def record_replays(
    setup: Setup,
    runs: Sequence[tuple[int | None, Replay]],
    out: str | os.PathLike,
    *,
    fps: int = DEFAULT_FPS,
    size: tuple[int, int] | None = None,
    hold: float = DEFAULT_HOLD,
    preset: str = PRESET,
    tune: str | None = TUNE,
) -> RecordSummary:
    """Film episodes already driven on `setup` ((generation, Replay) items) into one MP4:
    `size` the frame (width, height) [px] (default: the world at one pixel per px), `hold`
    [s] the last frame's pause; `preset` and `tune` are libx264's (`tune` None or "none":
    none)."""
    if fps < 1:
        raise ValueError(f"fps must be >= 1 (got {fps})")
    started = time.perf_counter()
    display.ensure_video_driver()
    renderer = Renderer(setup.track, size=size, exclusive=True)
    framer = Framer(setup, runs[0][1].total if runs else 0.0)
    held = max(0, round(hold * fps))
    episodes = []
    tune = None if tune in (None, "none") else tune
    with Mp4Writer(out, renderer.size, fps, preset=preset, tune=tune) as writer:
        for generation, run in runs:
            framer.generation = generation
            first = writer.frames

            def emit(snapshot: Snapshot) -> None:
                surface = renderer.draw(snapshot)
                writer.write_surface(surface, renderer.changed)

            film_replay(run, framer, emit)
            writer.repeat(held)
            outcome = run.outcome
            episodes.append(
                EpisodeResult(
                    generation=generation,
                    ticks=int(outcome.ticks[0]),
                    frames=writer.frames - first,
                    result=result_label(outcome, run.max_ticks),
                    success=bool(outcome.success[0]),
                    collided=bool(outcome.collided[0]),
                    fitness=float(outcome.fitness[0]),
                    progress=float(outcome.progress[0] / run.total) if run.total > 0 else 1.0,
                )
            )
        frames = writer.frames
    return RecordSummary(
        Path(out), frames, renderer.size, fps, time.perf_counter() - started, tuple(episodes)
    )


def record_best(
    best_yaml: str | os.PathLike,
    out: str | os.PathLike,
    *,
    track: str | os.PathLike | None = None,
    fps: int = DEFAULT_FPS,
    size: tuple[int, int] | None = None,
    seed: int | None = None,
    hold: float = DEFAULT_HOLD,
    overrides: list[str] | tuple[str, ...] = (),
    preset: str = PRESET,
    tune: str | None = TUNE,
) -> RecordSummary:
    """Film the chromosome of best.yaml (or of a run folder) for one episode into `out`.

    `track` replaces the track it was trained on; `size` is the frame (width, height) [px]
    (default: the world at one pixel per px), rounded up to even sides; `seed` None replays
    the training episode's own sensor noise.
    """
    controller = load_controller(best_yaml, track, seed, overrides)
    run = replay(Simulation(controller.setup, 1), controller.genes, controller.noise)
    return record_replays(
        controller.setup,
        [(controller.generation, run)],
        out,
        fps=fps,
        size=size,
        hold=hold,
        preset=preset,
        tune=tune,
    )
