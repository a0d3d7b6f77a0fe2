"""A saved driver on a set of tracks: `symnav evaluate --tracks`, the suites' `evaluate`
entries and `api.evaluate_policy`'s report (the sets are app/setup/track_sets.py's)."""

from __future__ import annotations

import dataclasses
import os
import sys
from collections.abc import Callable, Iterator

import numpy as np

from symnav.agents.episode import Setup, Simulation
from symnav.agents.seeding import evaluation_seeds
from symnav.agents.success import SuccessRule
from symnav.app.replay.controller import Controller, load_controller
from symnav.app.setup.track_sets import track_loaders
from symnav.tracks.model import ParamError

MAX_NOISE_SEEDS = 1000  # [draws] noise draws of one track in an evaluation


def setups_on(controller: Controller, spec: str) -> Iterator[tuple[str, Setup]]:
    """(name, the controller's set-up on that track) for every track of the set `spec`, each
    track loaded (or generated) only when its turn comes."""
    for name, load in track_loaders(spec):
        track = load(controller.setup.vehicle.footprint)
        yield name, dataclasses.replace(controller.setup, track=track)


def evaluate_on(
    best: str | os.PathLike,
    spec: str,
    *,
    noise_seeds: int = 1,
    seed: int | None = None,
    overrides: list[str] | tuple[str, ...] = (),
    progress: Callable[[int, int, str], None] | None = None,
) -> dict:
    """Drive the chromosome of `best` on every track of the set `spec`, `noise_seeds` times
    each: {"tracks", "success_rate", "mean_progress_fraction", "per_track": [{"track",
    "noise_seed", "success", "progress_fraction", "ticks"}, ...]}.

    With one draw, success_rate is the share of the tracks whose goal it reached. With K
    draws a track counts as driven, as in training (agents/success.py), when the goal is
    reached on at least SuccessRule.rate of its draws: success_rate is the share of tracks so
    driven, and the result adds "drive_success_rate" (the share of all drives that reached the
    goal), "goal_rates" (per track, in order) and "success_rule".

    With one draw, every track is driven with the noise seed of the training episode on its
    first track (or `seed`'s); with K draws, draw k uses SeedSequence(seed or 0, spawn_key=(k,)).
    (A driver trained on a set drove its track t >= 1 with `seeding.on_track(seed, t)`: with a
    noisy sensor, its results there replay with that seed, not with this one.)
    """
    if not 1 <= noise_seeds <= MAX_NOISE_SEEDS:
        raise ParamError(
            "noise_seeds", f"must be between 1 and {MAX_NOISE_SEEDS} (got {noise_seeds})"
        )
    controller = load_controller(best, None, seed, overrides)
    count = len(track_loaders(spec))  # (names only: nothing is loaded yet)
    if noise_seeds == 1:
        draws = [controller.noise]
    else:
        draws = evaluation_seeds(seed or 0, noise_seeds)
    genes = np.repeat(controller.genes[None, :], noise_seeds, axis=0)
    rows = []
    for i, (name, setup) in enumerate(setups_on(controller, spec)):
        if progress is not None:
            progress(i, count, name)
        simulation = Simulation(setup, noise_seeds)
        outcome = simulation.run(genes, draws)
        total = simulation.total
        for k in range(noise_seeds):
            fraction = float(outcome.progress[k] / total) if total > 0 else 1.0
            rows.append(
                {
                    "track": name,
                    "noise_seed": None if noise_seeds == 1 else k,
                    "success": bool(outcome.success[k]),
                    "progress_fraction": fraction,
                    "ticks": int(outcome.ticks[k]),
                }
            )
    return set_report(rows, count, noise_seeds)


def set_report(rows: list[dict], tracks: int, noise_seeds: int) -> dict:
    """The report of drives `rows` ({"track", "noise_seed", "success", "progress_fraction",
    "ticks"}), `noise_seeds` a track in order, on a set of `tracks` (see `evaluate_on`)."""
    result = {
        "tracks": tracks,
        "success_rate": float(np.mean([r["success"] for r in rows])),
        "mean_progress_fraction": float(np.mean([r["progress_fraction"] for r in rows])),
        "per_track": rows,
    }
    if noise_seeds > 1:  # a track is driven when the goal holds on the rule's share of draws
        rule = SuccessRule()
        rates = [
            float(np.mean([r["success"] for r in rows[t * noise_seeds : (t + 1) * noise_seeds]]))
            for t in range(len(rows) // noise_seeds)
        ]
        result |= {
            "success_rate": float(np.mean([rule.confirms(rate) for rate in rates])),
            "drive_success_rate": result["success_rate"],
            "success_rule": {"noise_seeds": noise_seeds, "rate": rule.rate},
            "goal_rates": rates,
        }
    return result


def say_progress(i: int, n: int, name: str) -> None:
    """A progress line on stderr for a long evaluation (every tenth track)."""
    if n >= 10 and i % max(1, n // 10) == 0:
        print(f"evaluating track {i + 1}/{n} ({name}) ...", file=sys.stderr)
