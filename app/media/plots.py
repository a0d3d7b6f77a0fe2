"""`symnav plot RUN_DIR`: the paper's three pictures of a run, as PNGs in its folder.

- fitness.png: best, mean and median fitness per generation, the first success marked;
- trajectory.png: the track, the best car's path and its outline every few ticks
  ("vehicle maneuvering steps");
- steering.png: the best car's steering angle [deg] against tick.

The best car is best.yaml's chromosome driven again on the run's track, with the sensor
noise of its training episode (as `symnav evaluate` and `symnav record` do). matplotlib is imported
inside the functions and only its Agg canvas is used (no pyplot, no window, no global
figure state), so importing this module stays light and it works headless.
"""

from __future__ import annotations

import io
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from symnav.agents.episode import Simulation
from symnav.app.replay.controller import (
    Controller,
    ControllerError,
    Replay,
    load_controller,
    replay,
    result_label,
)
from symnav.app.runs.history import HistoryRow, first_success, read_history, read_per_track
from symnav.app.runs.run_folder import (
    BEST,
    FITNESS_PLOT,
    HELD_OUT_PLOT,
    HISTORY,
    PER_TRACK,
    STEERING_PLOT,
    TRAJECTORY_PLOT,
)
from symnav.tracks.geometry import box_corners
from symnav.tracks.infra.atomic_file import check_target, write_bytes_atomic
from symnav.tracks.model import ParamError, Track

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

DPI = 120
OUTLINES = 30  # about this many car outlines along the trajectory


def warm_up() -> None:
    """Import matplotlib's Agg canvas, so that the first plot does not wait for it."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: F401
    from matplotlib.figure import Figure  # noqa: F401


def whole_ticks(axis) -> None:
    """Ticks at whole numbers only, on an axis of generations (never 1.5)."""
    from matplotlib.ticker import MaxNLocator

    axis.set_major_locator(MaxNLocator(integer=True))


def new_figure(width_in: float, height_in: float) -> Figure:
    """A matplotlib Figure on the Agg canvas (no pyplot, no GUI), `width_in` x `height_in` in."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width_in, height_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def _save(figure: Figure, path: Path) -> Path:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    write_bytes_atomic(path, buffer.getvalue())
    return path


def fitness_figure(history: list[HistoryRow], on_set: bool = False) -> Figure:
    """Best, mean and median fitness per generation; the first success marked. `on_set`: a
    run on a set of tracks, whose fitness is a fraction of the best possible."""
    from matplotlib.ticker import MaxNLocator

    figure = new_figure(7.0, 4.0)
    ax = figure.add_subplot()
    gens = np.array([r.generation for r in history])
    for key, label, style in (
        ("best_fitness", "best", dict(color="tab:blue", lw=2.0)),
        ("mean_fitness", "mean", dict(color="tab:orange", lw=1.2)),
        ("median_fitness", "median", dict(color="tab:green", lw=1.2, ls="--")),
    ):
        values = np.array([getattr(r, key) for r in history], dtype=float)
        values[~np.isfinite(values)] = np.nan
        ax.plot(gens, values, label=label, marker="." if len(gens) < 40 else None, **style)
    found = first_success(history)
    first = history[[r.generation for r in history].index(found)] if found else None
    if first is not None:
        ax.axvline(first.generation, color="tab:red", lw=1.0, ls=":")
        ax.plot([first.generation], [first.best_fitness], "*", color="tab:red", ms=14,
                label=f"first success (generation {first.generation})")  # fmt: skip
    ax.set_xlabel("generation")
    whole_ticks(ax.xaxis)
    ax.set_ylabel(
        "fitness / best possible, over the tracks [1]" if on_set else "fitness [px²/tick]"
    )
    ax.set_title("fitness per generation" + ("" if first else " (no success yet)"))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    if len(gens):
        ax.set_xlim(gens.min() - 0.5, gens.max() + 0.5)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    return figure


def draw_track(ax: Axes, track: Track) -> None:
    """Walls, obstacles, the start (green) and the goal (red) in world px, y down."""
    from matplotlib.patches import Circle, Rectangle

    w, h = track.size
    ax.add_patch(Rectangle((0, 0), w, h, facecolor="white", edgecolor="black", lw=2))
    for ob in track.obstacles:
        ax.add_patch(Rectangle((ob.x, ob.y), ob.width, ob.height, facecolor="0.6",
                               edgecolor="black", lw=0.8))  # fmt: skip
    for line in track.walls:
        xy = np.asarray(line, dtype=float)
        ax.plot(xy[:, 0], xy[:, 1], color="black", lw=1.6, solid_capstyle="round")
    g = track.goal
    ax.add_patch(Circle(g.position, g.radius, facecolor="#ffd6d6", edgecolor="red", lw=1.2))
    ax.plot(*g.position, "o", color="red", ms=4)
    s = track.start
    tip = np.array(s.position) + 0.6 * track.lane_width * np.array(
        (math.cos(s.heading), math.sin(s.heading))
    )
    ax.annotate("", xy=tip, xytext=s.position, arrowprops=dict(arrowstyle="->", color="green"))
    ax.plot(*s.position, "o", color="green", ms=6)
    ax.set_xlim(-0.01 * w, 1.01 * w)
    ax.set_ylim(1.01 * h, -0.01 * h)  # screen convention: y grows downwards
    ax.set_aspect("equal")


def trajectory_figure(controller: Controller, run: Replay) -> Figure:
    """The track with the car's path and its outline every few ticks."""
    from matplotlib.patches import Polygon

    track, vehicle = controller.setup.track, controller.setup.vehicle
    w, h = track.size
    width_in = 9.0
    figure = new_figure(width_in, max(2.5, width_in * h / w + 0.6))
    ax = figure.add_subplot()
    draw_track(ax, track)
    poses = run.poses
    step = vehicle.speed * vehicle.dt  # [px/tick]
    car_ticks = math.ceil(vehicle.length / step) if step > 0 else 1  # a car length apart
    every = max(1, math.ceil(run.ticks / OUTLINES), car_ticks // 2)
    for k in range(0, len(poses), every):
        corners = box_corners(*poses[k, :3], vehicle.length, vehicle.width)
        ax.add_patch(Polygon(corners, closed=True, fill=False, edgecolor="tab:blue", lw=0.7,
                             alpha=0.75))  # fmt: skip
    last = box_corners(*poses[-1, :3], vehicle.length, vehicle.width)
    crashed = bool(run.outcome.collided[0])
    ax.add_patch(Polygon(last, closed=True, facecolor="0.6" if crashed else "tab:blue",
                         edgecolor="black", lw=1.0, alpha=0.9))  # fmt: skip
    ax.plot(poses[:, 0], poses[:, 1], color="tab:orange", lw=1.5)
    result = result_label(run.outcome, run.max_ticks)
    generation = "" if controller.generation is None else f"generation {controller.generation}, "
    ax.set_title(
        f"{track.name}: {generation}{result} after {run.ticks} ticks, "
        f"progress {100 * run.best[-1] / run.total:.1f} %, outline every {every} ticks"
        if run.total > 0
        else f"{track.name}: {generation}{result} after {run.ticks} ticks"
    )
    ax.set_xlabel("x [px]")
    ax.set_ylabel("y [px]")
    return figure


def steering_figure(controller: Controller, run: Replay) -> Figure:
    """Steering angle [deg] against tick, with the steering limits."""
    figure = new_figure(7.0, 3.5)
    ax = figure.add_subplot()
    ticks = np.arange(1, run.ticks + 1)
    ax.plot(ticks, np.degrees(run.poses[1:, 3]), color="tab:blue", lw=1.2)
    limit = controller.setup.vehicle.max_steer_deg
    for y in (-limit, limit):
        ax.axhline(y, color="0.5", lw=0.8, ls="--")
    ax.axhline(0.0, color="0.7", lw=0.6)
    ax.set_ylim(-1.1 * limit, 1.1 * limit)
    ax.set_xlim(0, max(1, run.ticks))
    ax.set_xlabel("tick")
    ax.set_ylabel("steering angle [deg]")
    ax.set_title("steering angle (positive turns clockwise on screen)")
    ax.grid(True, alpha=0.3)
    return figure


MAX_GRID_TRACKS = 100  # tracks drawn in one held-out grid


def held_out_figure(controller: Controller, runs: list[tuple[Track, Replay]]) -> Figure:
    """Every track of a held-out set in a grid, each with the car's path: green where it
    reached the goal, red where it crashed (a cross at the crash), orange where its episode
    ended otherwise (the tick cap or a stall)."""
    cols = max(1, math.ceil(math.sqrt(len(runs))))
    rows = math.ceil(len(runs) / cols)
    figure = new_figure(2.6 * cols, 2.1 * rows + 0.5)
    reached = 0
    for k, (track, run) in enumerate(runs):
        ax = figure.add_subplot(rows, cols, k + 1)
        draw_track(ax, track)
        result = result_label(run.outcome, run.max_ticks)
        color = {"goal": "tab:green", "crashed": "tab:red"}.get(result, "tab:orange")
        reached += result == "goal"
        ax.plot(run.poses[:, 0], run.poses[:, 1], color=color, lw=1.4)
        if result == "crashed":
            ax.plot(*run.poses[-1, :2], "x", color="tab:red", ms=9, mew=2.5)
        fraction = run.best[-1] / run.total if run.total > 0 else 1.0
        ax.set_title(f"{track.name}\n{result}, {100 * fraction:.0f} %", fontsize=7)
        ax.set_xticks([])
        ax.set_yticks([])
    figure.suptitle(
        f"{reached} of {len(runs)} held-out tracks reached (green goal, red crash, orange "
        "tick cap or stall)",
        fontsize=10,
    )
    return figure


def plot_held_out(
    run_dir: str | os.PathLike,
    spec: str,
    *,
    seed: int | None = None,
    overrides: list[str] | tuple[str, ...] = (),
) -> Path:
    """Drive the run's best on every track of the set `spec` and draw them all into
    `run_dir/held_out.png` (see `held_out_figure`); at most MAX_GRID_TRACKS tracks."""
    from symnav.app.replay.evaluation import setups_on
    from symnav.app.setup.track_sets import track_loaders

    folder = Path(run_dir)
    out = check_target(folder / HELD_OUT_PLOT)  # before the work: refused at once
    controller = load_controller(folder, seed=seed, overrides=overrides)
    count = len(track_loaders(spec))
    if count > MAX_GRID_TRACKS:
        raise ParamError("tracks", f"a grid draws at most {MAX_GRID_TRACKS} tracks (got {count})")
    runs = [
        (setup.track, replay(Simulation(setup, 1), controller.genes, controller.noise))
        for _, setup in setups_on(controller, spec)
    ]
    return _save(held_out_figure(controller, runs), out)


def plot_run(
    run_dir: str | os.PathLike,
    *,
    seed: int | None = None,
    overrides: list[str] | tuple[str, ...] = (),
    replayed: tuple[Controller, Replay] | None = None,
) -> list[Path]:
    """Write fitness.png, and with a best.yaml trajectory.png and steering.png, into `run_dir`.

    `replayed` is the best's controller and its episode when the caller drove it already (a
    run's end, which films the same episode): best.yaml is then not read again.

    Returns the paths written. Raises `ControllerError` when the folder has no history.csv,
    `RunFileError` for a damaged history.csv or best.yaml, and `TrackFormatError` when the
    run's track cannot be loaded.
    """
    folder = Path(run_dir)
    history_path = folder / HISTORY
    if not history_path.is_file():
        raise ControllerError(str(folder), "not a run folder (no history.csv)")
    history = read_history(history_path)  # RunFileError names the file, line and field
    has_best = os.path.lexists(folder / BEST)  # (one that is no file is refused below)
    names = (FITNESS_PLOT, TRAJECTORY_PLOT, STEERING_PLOT) if has_best else (FITNESS_PLOT,)
    for name in names:  # every output checked before the first is written
        check_target(folder / name)
    per_track = folder / PER_TRACK
    on_set = os.path.lexists(per_track) and (
        len({r.track for r in read_per_track(per_track) if r.generation == 1}) > 1
    )
    written = [_save(fitness_figure(history, on_set), folder / FITNESS_PLOT)]
    if not has_best:
        return written
    if replayed is None:
        controller = load_controller(folder, seed=seed, overrides=overrides)
        run = replay(Simulation(controller.setup, 1), controller.genes, controller.noise)
    else:
        controller, run = replayed
    written.append(_save(trajectory_figure(controller, run), folder / TRAJECTORY_PLOT))
    written.append(_save(steering_figure(controller, run), folder / STEERING_PLOT))
    return written
