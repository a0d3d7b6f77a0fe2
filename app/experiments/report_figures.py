"""The report's pictures, drawn from its runs' folders: generations to success, fitness, the
held-out curve, the held-out drives, each as PNG bytes, and the films it embeds."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from symnav.app.experiments.suite import (
    Experiment,
)
from symnav.app.runs.history import read_history
from symnav.app.runs.run_folder import BEST_FILM, HISTORY
from symnav.tracks.builtin import set_folder

VIDEO_SIZE = (580, 380)  # [px] the report's films: half the world, a quarter of the pixels


def _png(figure) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def _generations_figure(exp: Experiment, rows: list[dict], limit: int):
    """Generations to success per setting and kind, one point a seed (censored: a hollow
    triangle above the limit, or, where a car-tick budget stopped the runs, above the largest
    count), the median as a bar."""
    from symnav.app.media.plots import new_figure, whole_ticks

    budgeted = any(row.get("car_tick_budget") for row in rows)
    found = [v for row in rows for v in row["generations_to_success"] if v is not None]
    above = 1.15 * max(found, default=1) if budgeted else 1.08 * limit

    figure = new_figure(max(4.0, 0.9 * len(exp.settings) + 2.0), 3.4)
    ax = figure.add_subplot()
    colours = {"symmetric": "tab:blue", "unconstrained": "tab:orange"}
    width = 0.6 / max(1, len(exp.kinds))
    for k, kind in enumerate(exp.kinds):
        for s, setting in enumerate(exp.settings):
            row = next(r for r in rows if r["setting"] == setting.name and r["kind"] == kind)
            x = s + (k - (len(exp.kinds) - 1) / 2) * width
            values = row["generations_to_success"]
            spread = np.linspace(-width / 4, width / 4, max(1, len(values)))
            for v, dx in zip(values, spread):
                if v is None:
                    ax.plot(x + dx, above, "^", mfc="none", color=colours.get(kind, "k"))
                else:
                    ax.plot(x + dx, v, "o", color=colours.get(kind, "k"), alpha=0.8)
            if row["median"] is not None:
                ax.hlines(row["median"], x - width / 2.5, x + width / 2.5, color="black", lw=2)
        ax.plot([], [], "o", color=colours.get(kind, "k"), label=kind)
    if not budgeted:
        ax.axhline(limit, color="0.6", ls=":", lw=1)
    ax.set_xticks(range(len(exp.settings)), [s.name for s in exp.settings], fontsize=8)
    ax.set_ylabel("generations to success")
    whole_ticks(ax.yaxis)
    within = "the car-tick budget" if budgeted else limit
    ax.set_title(f"{exp.id} (bar: median; ▲: no success within {within})", fontsize=9)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(True, axis="y", alpha=0.3)
    return figure


def _fitness_figure(exp: Experiment, out: Path, rows: list[dict]):
    """Best fitness per generation on the experiment's first setting: the median over seeds
    and the band between the quartiles, per kind. A run that stopped at its success keeps its
    last value."""
    from symnav.app.media.plots import new_figure, whole_ticks

    setting = exp.settings[0].name
    figure = new_figure(6.0, 3.4)
    ax = figure.add_subplot()
    for kind in exp.kinds:
        row = next(r for r in rows if r["setting"] == setting and r["kind"] == kind)
        curves = [[h.best_fitness for h in read_history(out / rel / HISTORY)]
                  for rel in row["runs"]]  # fmt: skip
        curves = [c for c in curves if c]
        if not curves:
            continue
        length = max(len(c) for c in curves)
        grid = np.array([c + [c[-1]] * (length - len(c)) for c in curves])
        g = np.arange(1, length + 1)
        q1, median, q3 = np.percentile(grid, [25, 50, 75], axis=0)
        ax.plot(g, median, label=f"{kind} (median of {len(curves)} seeds)")
        ax.fill_between(g, q1, q3, alpha=0.25)
    ax.set_xlabel("generation")
    whole_ticks(ax.xaxis)
    ax.set_ylabel("best fitness [px²/tick]")
    ax.set_title(f"{exp.id}: best fitness per generation on {setting} (band: quartiles)",
                 fontsize=9)  # fmt: skip
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return figure


def _curve_figure(exp: Experiment, lines: list[dict]):
    """Held-out success against the settings' x: a panel per evaluate entry, in it a line per
    kind (the mean over seeds, the band a 95 % bootstrap interval of it); a log x axis when
    every x is positive."""
    from symnav.app.media.plots import new_figure

    if not any(line["points"] for line in lines):
        return None
    entries = list(dict.fromkeys(line["track"] for line in lines))
    figure = new_figure(2.3 * len(entries) + 0.6, 3.0)
    axes = figure.subplots(1, len(entries), sharey=True, squeeze=False)[0]
    colours = {"symmetric": "tab:blue", "unconstrained": "tab:orange"}
    xs = sorted({s.x for s in exp.settings})
    for ax, entry in zip(axes, entries):
        for line in lines:
            if line["track"] != entry or not line["points"]:
                continue
            x = [p["x"] for p in line["points"]]
            colour = colours.get(line["kind"], "k")
            ax.plot(x, [p["mean"] for p in line["points"]], marker="o", ms=3, color=colour,
                    label=line["kind"])  # fmt: skip
            low, high = [p["low"] for p in line["points"]], [p["high"] for p in line["points"]]
            ax.fill_between(x, low, high, color=colour, alpha=0.15)
        if xs[0] > 0:
            ax.set_xscale("log")
        ax.set_xticks(xs, [f"{x:g}" for x in xs])
        ax.minorticks_off()
        ax.set_ylim(-0.02, 1.02)
        ax.set_title(entry, fontsize=7)
        ax.set_xlabel(exp.curve, fontsize=8)
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("held-out success rate")
    axes[0].legend(fontsize=7, loc="best")
    figure.suptitle(f"{exp.id}: held-out success, mean over seeds (band: 95 % interval)",
                    fontsize=9)  # fmt: skip
    return figure


def _drive_figures(exp: Experiment, out: Path, rows: list[dict]):
    """The trajectory and the steering of the first winning run's best on its training track
    and on each single track it was evaluated on (map6-map9 in the paper's suite)."""
    from symnav.agents.episode import Simulation
    from symnav.app.media.plots import draw_track, new_figure
    from symnav.app.replay.controller import load_controller, replay

    winner = next(
        (rel for r in rows if r["experiment"] == exp.id
         for rel, v in zip(r["runs"], r["generations_to_success"]) if v is not None), None,
    )  # fmt: skip
    if winner is None:
        return None, None

    def single(entry: str) -> bool:  # one track, not a set: generated, a folder or `hand`
        return not entry.startswith("generated:") and "/" not in entry and not set_folder(entry)

    singles = [t for t in exp.evaluate if single(t)]
    tracks = [None, *singles]
    trajectories = new_figure(3.2 * len(tracks), 2.6)
    steering = new_figure(6.0, 3.0)
    ax_s = steering.add_subplot()
    for k, track in enumerate(tracks):
        controller = load_controller(out / winner, track)
        run = replay(Simulation(controller.setup, 1), controller.genes, controller.noise)
        ax = trajectories.add_subplot(1, len(tracks), k + 1)
        draw_track(ax, controller.setup.track)
        ok = bool(run.outcome.success[0])
        ax.plot(run.poses[:, 0], run.poses[:, 1], color="tab:green" if ok else "tab:red", lw=1.4)
        name = controller.setup.track.name
        ax.set_title(f"{name}: {'goal' if ok else 'crashed'}", fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
        ax_s.plot(np.degrees(run.poses[1:, 3]), lw=1, label=name)
    trajectories.suptitle(f"{exp.id}: best of {winner}", fontsize=8)
    ax_s.set_xlabel("tick")
    ax_s.set_ylabel("steering [deg]")
    ax_s.legend(fontsize=7)
    ax_s.grid(True, alpha=0.3)
    return trajectories, steering


def _video(exp: Experiment, out: Path, rows: list[dict], videos: bool) -> str | None:
    """best.mp4 of the experiment's first winning run, relative; filmed now when missing,
    unless `videos` is off (then only a film already there is shown)."""
    from symnav.app.media import record

    for row in rows:
        if row["experiment"] != exp.id:
            continue
        for rel, v in zip(row["runs"], row["generations_to_success"]):
            if v is None:
                continue
            mp4 = out / rel / BEST_FILM
            if not mp4.is_file():
                if not videos:
                    return None
                record.record_best(out / rel, mp4, size=VIDEO_SIZE)
            return f"{rel}/best.mp4"
    return None
