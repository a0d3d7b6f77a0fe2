"""What a finished run's end makes from its best: the film best.mp4, the three plots and,
with run.record_every, progress.mp4, all of one episode driven once."""

from __future__ import annotations

import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from symnav.agents.episode import Setup, Simulation
from symnav.app.replay.controller import Controller, load_controller, replay
from symnav.app.runs.checkpoint import Leaders
from symnav.app.runs.run_folder import BEST, BEST_FILM, FITNESS_PLOT, PROGRESS_FILM
from symnav.app.setup.sections import RunSection
from symnav.app.training.reporter import Reporter, say_always
from symnav.tracks.infra import signals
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
    the plots are drawn on a second thread while the videos are filmed (matplotlib's drawing
    and the H.264 encoder's thread share the two cores the filming leaves). `warming` is
    the thread of `warm_up_recording`, joined first."""
    from symnav.app.media import plots, record

    try:
        if warming is not None:
            warming.join()
        driver = driver or load_controller(folder / BEST)
        episode = replay(Simulation(driver.setup, 1), driver.genes, driver.noise)
        with ThreadPoolExecutor(1, thread_name_prefix="plots") as pool:
            plotted = pool.submit(plots.plot_run, folder, replayed=(driver, episode))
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
    except (SourceError, record.EncoderError, OSError) as exc:
        print(f"symnav train: the run is complete but recording failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        say_always(
            reporter,
            f"recording stopped by {getattr(exc, 'name', 'Ctrl-C')}; the run is complete: "
            f"symnav train --resume {folder} records it",
        )
        return signals.exit_status(exc)
    return 0


def recording_missing(run: RunSection, folder: Path) -> bool:
    """True when run.record is on and best.mp4 or a plot of a finished run is missing."""
    names = (BEST_FILM, FITNESS_PLOT) + ((PROGRESS_FILM,) if run.record_every else ())
    return run.record and not all((folder / n).is_file() for n in names)


def warm_up_recording() -> None:
    """Import and compile what the recording and the plots at a run's end need. A failure
    is left for the recording itself to meet and report (it does the same work again)."""
    try:
        from symnav.app.media import plots, record

        record.warm_up()
        plots.warm_up()
    except Exception:  # noqa: BLE001  (reported by record_run, which imports the same again)
        pass
