"""What a finished run's end makes from its best: the film best.mp4, the three plots and,
with run.record_every, progress.mp4, all of one episode driven once."""

from __future__ import annotations

import sys
import threading
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

from symnav.agents.episode import Setup, Simulation
from symnav.agents.evaluate import detached_pool, kill_pool, stop_signals_held
from symnav.app.replay.controller import Controller, load_controller, replay
from symnav.app.runs.checkpoint import Leaders
from symnav.app.runs.run_folder import (
    BEST,
    BEST_FILM,
    FITNESS_PLOT,
    PROGRESS_FILM,
    STEERING_PLOT,
    TRAJECTORY_PLOT,
)
from symnav.app.setup.sections import RunSection
from symnav.app.training.reporter import Reporter, say_always
from symnav.tracks.infra import signals
from symnav.tracks.infra.atomic_file import OutputPathError, leftover_temporaries
from symnav.tracks.infra.located_yaml import SourceError


def record_run(
    folder: Path,
    run: RunSection,
    setup: Setup,
    driver: Controller | None,
    leaders: Leaders,
    reporter: Reporter,
    warming: threading.Thread | None = None,
) -> int:
    """best.mp4, the plots and, with run.record_every, progress.mp4 of the run in `folder`;
    returns the exit status (1: recording failed, the run is complete).

    `driver` is the best as the trainer holds it (None: read back from best.yaml, for a
    resumed finished run). Its episode is driven once and feeds the film and the plots;
    the plots are drawn in a process of their own while the videos are filmed: matplotlib
    holds Python's lock while it draws, which the film's drawing needs too (on a thread of
    this process the main job took 1.11 times as long: docs/performance.md). `warming` is
    the thread of `warm_up_recording`, joined first."""
    from symnav.app.media import record

    plotter: ProcessPoolExecutor | None = None
    try:
        plotter = _plotter()  # it imports matplotlib while this process drives the episode
        if warming is not None:
            warming.join()
        driver = driver or load_controller(folder / BEST)
        episode = replay(Simulation(driver.setup, 1), driver.genes, driver.noise)
        plotted = plotter.submit(_draw_plots, folder, (driver, episode))
        reporter.line(f"recording {folder / BEST_FILM} ...")
        summary = record.record_replays(
            driver.setup, [(driver.generation, episode)], folder / BEST_FILM
        )
        reporter.line(f"  {summary.frames} frames in {summary.seconds:.1f} s")
        if run.record_every:
            items = leaders.every(run.record_every, run.seed)
            reporter.line(f"recording {folder / PROGRESS_FILM} ({len(items)} episodes) ...")
            record.record_episodes(setup, items, folder / PROGRESS_FILM)
        for path in plotted.result():
            reporter.line(f"wrote {path}")
        plotter.shutdown(wait=True)  # idle: it ends when told to
    except (
        SourceError, OutputPathError, PlotsFailed, record.EncoderError, OSError, BrokenProcessPool
    ) as exc:  # fmt: skip
        reason = exc if not isinstance(exc, BrokenProcessPool) else "the plots' process died"
        print(f"symnav train: the run is complete but recording failed: {reason}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        say_always(
            reporter,
            f"recording stopped by {getattr(exc, 'name', 'Ctrl-C')}; the run is complete: "
            f"symnav train --resume {folder} records it",
        )
        return signals.exit_status(exc)
    finally:
        if plotter is not None:
            _stop(plotter, folder)
    return 0


class PlotsFailed(Exception):
    """The plots' process could not draw a plot: its one-line reason (a SourceError does not
    survive the trip back between processes; its text does)."""


def _draw_plots(folder: Path, replayed: tuple) -> list[Path]:
    """`plots.plot_run` in the plots' process, its input errors sent back as PlotsFailed."""
    from symnav.app.media import plots

    try:
        return plots.plot_run(folder, replayed=replayed)
    except (SourceError, OutputPathError) as exc:
        raise PlotsFailed(str(exc)) from None


def _plotter() -> ProcessPoolExecutor:
    """A spawned process for the plots, started now, deaf to the stop signals (this process
    decides) and mortal with this one."""
    from symnav.app.media import plots

    pool = detached_pool(1)
    with stop_signals_held():
        pool.submit(plots.warm_up)  # (a pool spawns its process on the first submit)
    return pool


def _stop(plotter: ProcessPoolExecutor, folder: Path) -> None:
    """End the plots' process at once, if it was not shut down already (a failed film, a
    stop): killed, and the temporary file of the plot it was writing removed."""
    kill_pool(plotter)
    plots = {FITNESS_PLOT, TRAJECTORY_PLOT, STEERING_PLOT}
    for leftover in leftover_temporaries(folder):
        if any(leftover.name.startswith(f".{name}.") for name in plots):
            leftover.unlink(missing_ok=True)


def recording_missing(run: RunSection, folder: Path) -> bool:
    """True when run.record is on and best.mp4 or a plot of a finished run is missing."""
    names = (BEST_FILM, FITNESS_PLOT) + ((PROGRESS_FILM,) if run.record_every else ())
    return run.record and not all((folder / n).is_file() for n in names)


def warm_up_recording() -> None:
    """Import and compile what the recording at a run's end needs (its plots are drawn in a
    process of their own). A failure is left for the recording itself to meet and report (it
    does the same work again)."""
    try:
        from symnav.app.media import record

        record.warm_up()  # (the plots are drawn in a process of their own)
    except Exception:  # noqa: BLE001  (reported by record_run, which imports the same again)
        pass
